// The displayed form of one input mesh: a non-indexed copy for per-face colours, the welded vertex
// id of every corner (from the glb's _VERTEX_ID attribute), positions and normals by vertex id,
// and a BVH for picking. Built from the indexed geometry GLTFLoader gives for /meshes/{id}/geometry.

import { BufferAttribute, BufferGeometry, Color, DoubleSide, Mesh, MeshStandardMaterial, Vector3 } from 'three';
import { MeshBVH, acceleratedRaycast } from 'three-mesh-bvh';

const PREFIX = 'SurfaceMesh: ';
const BASE = new Color( 0xd8d4cc );

export class SurfaceMesh {

	constructor( indexedGeometry ) {

		const pos = indexedGeometry.getAttribute( 'position' );
		if ( ! pos ) throw new Error( PREFIX + 'geometry has no POSITION' );
		const idAttr = indexedGeometry.getAttribute( '_vertex_id' );
		const index = indexedGeometry.index;
		if ( ! index ) throw new Error( PREFIX + 'geometry is not indexed' );
		const n = pos.count;
		// Welded vertex id of each glTF vertex (identity when the attribute is missing).
		this.vertexIds = new Uint32Array( n );
		let maxId = - 1;
		for ( let i = 0; i < n; i ++ ) {

			const id = idAttr ? Math.round( idAttr.getX( i ) ) : i;
			this.vertexIds[ i ] = id;
			if ( id > maxId ) maxId = id;

		}

		this.vertexCount = maxId + 1;
		this.faceCount = index.count / 3;
		this.identityIds = this.vertexIds.every( ( id, i ) => id === i );
		indexedGeometry.computeVertexNormals();
		const nrm = indexedGeometry.getAttribute( 'normal' );
		this.positions = new Float32Array( this.vertexCount * 3 );
		this.normals = new Float32Array( this.vertexCount * 3 );
		this._glIndexOfId = new Int32Array( this.vertexCount ).fill( - 1 );
		for ( let i = 0; i < n; i ++ ) {

			const id = this.vertexIds[ i ];
			this._glIndexOfId[ id ] = i;
			this.positions.set( [ pos.getX( i ), pos.getY( i ), pos.getZ( i ) ], id * 3 );
			this.normals.set( [ nrm.getX( i ), nrm.getY( i ), nrm.getZ( i ) ], id * 3 );

		}

		// Non-indexed display geometry: corner c of face f is vertex 3f + c.
		const corners = index.count;
		const p = new Float32Array( corners * 3 );
		this.cornerIds = new Uint32Array( corners );
		for ( let c = 0; c < corners; c ++ ) {

			const gi = index.getX( c );
			this.cornerIds[ c ] = this.vertexIds[ gi ];
			p[ 3 * c ] = pos.getX( gi );
			p[ 3 * c + 1 ] = pos.getY( gi );
			p[ 3 * c + 2 ] = pos.getZ( gi );

		}

		const geometry = new BufferGeometry();
		geometry.setAttribute( 'position', new BufferAttribute( p, 3 ) );
		const colors = new Float32Array( corners * 3 );
		geometry.setAttribute( 'color', new BufferAttribute( colors, 3 ) );
		geometry.computeVertexNormals();
		geometry.boundsTree = new MeshBVH( geometry, { indirect: true } ); // keeps face order: faceIndex = display face
		geometry.computeBoundingBox();
		geometry.computeBoundingSphere();
		this.geometry = geometry;
		this.material = new MeshStandardMaterial( { vertexColors: true, flatShading: true, roughness: 0.85, metalness: 0.0, side: DoubleSide } );
		this.mesh = new Mesh( geometry, this.material );
		this.mesh.raycast = acceleratedRaycast;
		this.bbox = geometry.boundingBox.clone();
		this.radius = geometry.boundingSphere.radius;
		this.center = geometry.boundingSphere.center.clone();
		this.resetColors();
		indexedGeometry.dispose();

	}

	/** Position of a welded vertex id as a Vector3. */
	position( id, target = new Vector3() ) {

		if ( ! ( id >= 0 && id < this.vertexCount ) ) throw new Error( PREFIX + 'no vertex ' + id + ' (have ' + this.vertexCount + ')' );
		return target.fromArray( this.positions, id * 3 );

	}

	normal( id, target = new Vector3() ) {

		return target.fromArray( this.normals, id * 3 );

	}

	/** Nearest corner of the hit face: { vertexId, point }. */
	snap( faceIndex, point ) {

		let best = - 1, bestD = Infinity;
		const v = new Vector3();
		for ( let c = 0; c < 3; c ++ ) {

			const id = this.cornerIds[ 3 * faceIndex + c ];
			const d = this.position( id, v ).distanceToSquared( point );
			if ( d < bestD ) {

				bestD = d;
				best = id;

			}

		}

		return { vertexId: best, point: this.position( best ) };

	}

	/** Display faces around a vertex id (built on first use). */
	facesAround( id ) {

		if ( ! this._vertexFaces ) {

			const count = new Uint32Array( this.vertexCount + 1 );
			for ( const v of this.cornerIds ) count[ v + 1 ] ++;
			for ( let i = 0; i < this.vertexCount; i ++ ) count[ i + 1 ] += count[ i ];
			const faces = new Uint32Array( this.cornerIds.length );
			const fill = count.slice( 0, this.vertexCount );
			this.cornerIds.forEach( ( v, c ) => {

				faces[ fill[ v ] ++ ] = ( c / 3 ) | 0;

			} );
			this._vertexFaces = { start: count, faces };

		}

		const { start, faces } = this._vertexFaces;
		return faces.subarray( start[ id ], start[ id + 1 ] );

	}

	/** Centroid of a display face. */
	faceCentroid( f, target = new Vector3() ) {

		const a = new Vector3();
		target.set( 0, 0, 0 );
		for ( let k = 0; k < 3; k ++ ) target.add( this.position( this.cornerIds[ 3 * f + k ], a ) );
		return target.multiplyScalar( 1 / 3 );

	}

	/** Display face nearest to a point (BVH query), or -1. */
	locateFace( point ) {

		const hit = this.geometry.boundsTree.closestPointToPoint( point );
		return hit ? hit.faceIndex : - 1;

	}

	/** Nearest vertex id to a point by brute force (for points given as 3D coordinates). */
	nearestVertex( point ) {

		let best = - 1, bestD = Infinity;
		for ( let id = 0; id < this.vertexCount; id ++ ) {

			const dx = this.positions[ 3 * id ] - point[ 0 ], dy = this.positions[ 3 * id + 1 ] - point[ 1 ], dz = this.positions[ 3 * id + 2 ] - point[ 2 ];
			const d = dx * dx + dy * dy + dz * dz;
			if ( d < bestD ) {

				bestD = d;
				best = id;

			}

		}

		return best;

	}

	resetColors() {

		const colors = this.geometry.getAttribute( 'color' );
		for ( let c = 0; c < colors.count; c ++ ) colors.setXYZ( c, BASE.r, BASE.g, BASE.b );
		colors.needsUpdate = true;
		return this;

	}

	/**
	 * Colours faces by patch: facePatch[f] is the patch of display face f (ids at or past the
	 * display's face count are the server's refinement and are skipped); palette(patch) -> Color.
	 */
	colorFaces( facePatch, palette, highlightPatch = - 1 ) {

		const colors = this.geometry.getAttribute( 'color' );
		const n = Math.min( this.faceCount, facePatch.length );
		const c = new Color();
		for ( let f = 0; f < this.faceCount; f ++ ) {

			const patch = f < n ? facePatch[ f ] : - 1;
			if ( patch < 0 ) c.copy( BASE );
			else c.copy( palette( patch ) );
			if ( highlightPatch >= 0 && patch !== highlightPatch ) c.lerp( BASE, 0.75 );
			if ( patch === highlightPatch && highlightPatch >= 0 ) c.lerp( new Color( 0xff2020 ), 0.35 );
			for ( let k = 0; k < 3; k ++ ) colors.setXYZ( 3 * f + k, c.r, c.g, c.b );

		}

		colors.needsUpdate = true;
		return this;

	}

	dispose() {

		this.geometry.boundsTree = null;
		this.geometry.dispose();
		this.material.dispose();

	}

}

/** Distinct colours for patch ids (golden-ratio hue walk), the same on A and B. */
export function patchColor( i, target = new Color() ) {

	const h = ( i * 0.618033988749895 + 0.11 ) % 1;
	const s = 0.55 + 0.25 * ( ( i * 7 ) % 3 ) / 2;
	const l = 0.5 + 0.12 * ( ( i * 5 ) % 3 - 1 );
	return target.setHSL( h, s, l );

}
